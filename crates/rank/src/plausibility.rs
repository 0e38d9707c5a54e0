//! Scene plausibility (thesis §4.4.2): a weighted sum of penalties, smaller is more plausible.
//! P = w·P_deform (spatial, temporal) + w·P_residual (spatial, temporal) + w_col·P_col +
//! w_div·P_div + w_pref·P_pref, with the thesis weights 2.0 / 0.5, 2.0 / 0.5, 3.0, 1.0, 0.0.
//! Every term is reported so the user can re-weight and re-rank without regenerating.

use crate::{RankError, Result};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Weights of the five metrics (JSON keys as the field names; missing keys keep the defaults).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlausibilityWeights {
    pub deform_spatial: f64,
    pub deform_temporal: f64,
    pub residual_spatial: f64,
    pub residual_temporal: f64,
    pub collision: f64,
    pub diversity: f64,
    pub preference: f64,
}

impl Default for PlausibilityWeights {
    fn default() -> Self {
        Self {
            deform_spatial: 2.0,
            deform_temporal: 0.5,
            residual_spatial: 2.0,
            residual_temporal: 0.5,
            collision: 3.0,
            diversity: 1.0,
            preference: 0.0,
        }
    }
}

impl PlausibilityWeights {
    /// Reads weights from JSON text; errors name the file, line and column.
    pub fn from_json(text: &str, path: &Path) -> Result<Self> {
        let w: Self = serde_json::from_str(text).map_err(|e| RankError::File {
            path: path.to_path_buf(),
            what: format!(
                "line {} column {}: {e} (expected an object with numeric keys deform_spatial, \
                 deform_temporal, residual_spatial, residual_temporal, collision, diversity, \
                 preference)",
                e.line(),
                e.column()
            ),
        })?;
        for (k, v) in [
            ("deform_spatial", w.deform_spatial),
            ("deform_temporal", w.deform_temporal),
            ("residual_spatial", w.residual_spatial),
            ("residual_temporal", w.residual_temporal),
            ("collision", w.collision),
            ("diversity", w.diversity),
            ("preference", w.preference),
        ] {
            if !v.is_finite() {
                return Err(RankError::File {
                    path: path.to_path_buf(),
                    what: format!("'{k}' is {v}, expected a finite number"),
                });
            }
        }
        Ok(w)
    }
}

/// The raw measurements of one scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct SceneMeasures {
    /// Laplacian deformation energies of the spatial path edit and of the time warp.
    pub deform_spatial: f64,
    pub deform_temporal: f64,
    /// Residuals of Eqs. 4.6 (relative placement, m + rad) and 4.7 (synchronisation, s).
    pub residual_spatial: f64,
    pub residual_temporal: f64,
    /// Body-sphere inter-penetration between characters (m·s), see [`collision_penalty`].
    pub collision: f64,
    /// Event-clip ids the scene plays (repeats counted by P_div).
    pub clips: Vec<usize>,
}

/// Each weighted term and their sum.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct PlausibilityTerms {
    pub deform: f64,
    pub residual: f64,
    pub collision: f64,
    pub diversity: f64,
    pub preference: f64,
    pub total: f64,
}

/// P_div: how many event clips repeat one already played in the scene.
pub fn diversity_penalty(clips: &[usize]) -> f64 {
    let mut count: BTreeMap<usize, usize> = BTreeMap::new();
    for &c in clips {
        *count.entry(c).or_insert(0) += 1;
    }
    count.values().map(|&k| (k - 1) as f64).sum()
}

/// P_pref: minus the summed user preference of the clips played (preferred clips lower P).
pub fn preference_penalty(clips: &[usize], preference: &BTreeMap<usize, f64>) -> f64 {
    -clips.iter().filter_map(|c| preference.get(c)).sum::<f64>()
}

/// The weighted terms of one scene.
pub fn plausibility(
    m: &SceneMeasures,
    w: &PlausibilityWeights,
    preference: &BTreeMap<usize, f64>,
) -> PlausibilityTerms {
    let deform = w.deform_spatial * m.deform_spatial + w.deform_temporal * m.deform_temporal;
    let residual =
        w.residual_spatial * m.residual_spatial + w.residual_temporal * m.residual_temporal;
    let collision = w.collision * m.collision;
    let diversity = w.diversity * diversity_penalty(&m.clips);
    let preference = w.preference * preference_penalty(&m.clips, preference);
    PlausibilityTerms {
        deform,
        residual,
        collision,
        diversity,
        preference,
        total: deform + residual + collision + diversity + preference,
    }
}

/// The ranking prior from penalties: p_i ∝ exp(−(P_i − min P)/τ) with τ the standard deviation
/// of P (1 when all are equal). The thesis does not give this mapping; it keeps the order and
/// makes the prior independent of P's offset and scale.
pub fn prior_from_penalties(p: &[f64]) -> Vec<f64> {
    let n = p.len().max(1) as f64;
    let mean = p.iter().sum::<f64>() / n;
    let sd = (p.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    let tau = if sd > 1e-12 { sd } else { 1.0 };
    let min = p.iter().copied().fold(f64::INFINITY, f64::min);
    let e: Vec<f64> = p.iter().map(|x| (-(x - min) / tau).exp()).collect();
    let s: f64 = e.iter().sum();
    e.iter().map(|x| x / s).collect()
}

/// A body sphere in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    pub centre: DVec3,
    pub radius: f64,
}

/// Body spheres on the CMU skeleton: joint name and radius (m).
pub const BODY_SPHERES: [(&str, f64); 15] = [
    ("Hips", 0.14),
    ("Spine", 0.13),
    ("Spine1", 0.14),
    ("Neck", 0.07),
    ("Head", 0.11),
    ("LeftForeArm", 0.05),
    ("RightForeArm", 0.05),
    ("LeftHand", 0.05),
    ("RightHand", 0.05),
    ("LeftUpLeg", 0.08),
    ("RightUpLeg", 0.08),
    ("LeftLeg", 0.07),
    ("RightLeg", 0.07),
    ("LeftFoot", 0.06),
    ("RightFoot", 0.06),
];

/// Spheres at the named joints of one pose (`names[i]` is joint i's name; missing joints are
/// skipped).
pub fn body_spheres(names: &[String], world_positions: &[DVec3]) -> Vec<Sphere> {
    BODY_SPHERES
        .iter()
        .filter_map(|(n, r)| {
            let i = names.iter().position(|x| x == n)?;
            Some(Sphere {
                centre: *world_positions.get(i)?,
                radius: *r,
            })
        })
        .collect()
}

/// Penetration depth between two characters' spheres at one frame: Σ max(0, r_a + r_b − |c_a − c_b|).
pub fn penetration(a: &[Sphere], b: &[Sphere]) -> f64 {
    let mut s = 0.0;
    for x in a {
        for y in b {
            s += (x.radius + y.radius - (x.centre - y.centre).length()).max(0.0);
        }
    }
    s
}

/// A span of scene time in which two characters are meant to touch: both play the clips of one
/// of their interaction events (a punch landing, a grab). P_col leaves the pair out there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntendedContact {
    pub a: usize,
    pub b: usize,
    /// Scene time span (s), inclusive.
    pub from: f64,
    pub to: f64,
}

impl IntendedContact {
    fn covers(&self, i: usize, j: usize, t: f64) -> bool {
        ((self.a == i && self.b == j) || (self.a == j && self.b == i))
            && t >= self.from
            && t <= self.to
    }
}

/// P_col: `frames[f][c]` are character c's spheres at frame f (scene time `t0 + f·frame_time`);
/// the sum over frames and character pairs of the penetration depth, times the frame time (m·s).
/// Pairs inside one of the `intended` contacts at that time are not counted: the thesis
/// penalises collisions, and the contacts its interactions ask for are not collisions.
pub fn collision_penalty(
    frames: &[Vec<Vec<Sphere>>],
    t0: f64,
    frame_time: f64,
    intended: &[IntendedContact],
) -> f64 {
    let mut s = 0.0;
    for (f, chars) in frames.iter().enumerate() {
        let t = t0 + f as f64 * frame_time;
        for (i, a) in chars.iter().enumerate() {
            for (j, b) in chars.iter().enumerate().skip(i + 1) {
                if !intended.iter().any(|c| c.covers(i, j, t)) {
                    s += penetration(a, b);
                }
            }
        }
    }
    s * frame_time
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terms_weights_and_json() {
        let m = SceneMeasures {
            deform_spatial: 1.0,
            deform_temporal: 2.0,
            residual_spatial: 0.5,
            residual_temporal: 4.0,
            collision: 0.1,
            clips: vec![3, 4, 3, 3, 5],
        };
        let prefs = BTreeMap::from([(5, 2.0)]);
        let t = plausibility(&m, &PlausibilityWeights::default(), &prefs);
        assert!((t.deform - 3.0).abs() < 1e-12);
        assert!((t.residual - 3.0).abs() < 1e-12);
        assert!((t.collision - 0.3).abs() < 1e-12);
        assert_eq!(t.diversity, 2.0);
        assert_eq!(t.preference, 0.0);
        assert!((t.total - 8.3).abs() < 1e-12);
        let p = Path::new("w.json");
        let w =
            PlausibilityWeights::from_json(r#"{"preference": 1.5, "collision": 0}"#, p).unwrap();
        assert_eq!(w.deform_spatial, 2.0);
        let t = plausibility(&m, &w, &prefs);
        assert!((t.preference + 3.0).abs() < 1e-12 && t.collision == 0.0);
        let e = PlausibilityWeights::from_json("{\n \"colision\": 1}", p).unwrap_err();
        assert!(
            e.to_string().contains("w.json") && e.to_string().contains("line 2"),
            "{e}"
        );
    }

    #[test]
    fn sphere_penetration_and_prior() {
        let s = |x: f64, r: f64| Sphere {
            centre: DVec3::new(x, 1.0, 0.0),
            radius: r,
        };
        // Radii 0.2 + 0.1 at distance 0.25: 0.05 deep; a third far away.
        let frame = vec![vec![s(0.0, 0.2)], vec![s(0.25, 0.1)], vec![s(5.0, 0.1)]];
        let frames = [frame.clone(), frame];
        let p = collision_penalty(&frames, 0.0, 0.5, &[]);
        assert!((p - 0.05).abs() < 1e-12);
        // An intended contact of characters 1 and 0 over the second frame (t = 0.5) only.
        let hit = IntendedContact {
            a: 1,
            b: 0,
            from: 0.4,
            to: 0.6,
        };
        let p = collision_penalty(&frames, 0.0, 0.5, &[hit]);
        assert!((p - 0.025).abs() < 1e-12, "{p}");
        // The same span for another pair excludes nothing.
        let other = IntendedContact { a: 2, ..hit };
        assert!((collision_penalty(&frames, 0.0, 0.5, &[other]) - 0.05).abs() < 1e-12);
        let pr = prior_from_penalties(&[1.0, 2.0, 3.0]);
        assert!((pr.iter().sum::<f64>() - 1.0).abs() < 1e-12 && pr[0] > pr[1] && pr[1] > pr[2]);
        let sd = (2.0f64 / 3.0).sqrt();
        assert!((pr[0] / pr[1] - (1.0 / sd).exp()).abs() < 1e-9);
    }
}
