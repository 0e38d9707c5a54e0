//! The stage of thesis §3.2.1: a point light `l`, a screen plane `P = (n, d)` with a rectangle
//! sampled at a pixel resolution, a floor, and props that cast shadows too.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The rectangle of the screen plane `n·x = d` that becomes the shadow image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Screen {
    /// Unit normal, pointing towards the light.
    pub normal: Vec3,
    /// Plane constant `d` in `n·x = d`.
    pub offset: f32,
    /// Centre of the image rectangle (on the plane).
    pub center: Vec3,
    /// Image "up" direction (in the plane).
    pub up: Vec3,
    /// Rectangle size in metres.
    pub width: f32,
    pub height: f32,
    /// Image size in pixels.
    pub resolution: [u32; 2],
}

/// A box prop (platform, crate) standing on or above the floor; it casts a shadow.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxProp {
    pub center: Vec3,
    pub half_extents: Vec3,
    /// Rotation about the vertical axis, degrees.
    #[serde(default)]
    pub yaw_degrees: f32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stage {
    pub light: Vec3,
    pub screen: Screen,
    /// Height of the floor plane `y = floor_height`.
    #[serde(default)]
    pub floor_height: f32,
    #[serde(default)]
    pub props: Vec<BoxProp>,
    /// Where actors may stand: `[near, far]`, metres in front of the screen (along its normal).
    /// Omitted: [`Stage::DEFAULT_NEAR`] m to [`Stage::DEFAULT_FAR_SHARE`] of the way to the light.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor_region: Option<[f32; 2]>,
}

#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error("{path}: cannot read: {message}")]
    Io { path: String, message: String },
    #[error("{path}:{line}:{column}: {message}")]
    Syntax {
        path: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{path}: {field}: {expected}")]
    Invalid {
        path: String,
        field: &'static str,
        expected: String,
    },
}

impl Default for Stage {
    /// A 4 m × 4 m screen at z = −1 facing +z standing on the floor, 256² pixels, the light
    /// 8 m in front of it at chest height, actors standing between.
    fn default() -> Self {
        Self {
            light: Vec3::new(0.0, 1.3, 7.0),
            screen: Screen {
                normal: Vec3::Z,
                offset: -1.0,
                center: Vec3::new(0.0, 2.0, -1.0),
                up: Vec3::Y,
                width: 4.0,
                height: 4.0,
                resolution: [256, 256],
            },
            floor_height: 0.0,
            props: Vec::new(),
            floor_region: None,
        }
    }
}

impl Stage {
    pub fn read_json(path: &Path) -> Result<Self, StageError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| StageError::Io {
            path: name.clone(),
            message: e.to_string(),
        })?;
        Self::parse_json(&text, &name)
    }

    pub fn parse_json(text: &str, name: &str) -> Result<Self, StageError> {
        let stage: Stage = serde_json::from_str(text).map_err(|e| StageError::Syntax {
            path: name.to_owned(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        stage.validate(name)?;
        Ok(stage)
    }

    /// Checks the geometric invariants: unit normal, a rectangle on the plane, the light in
    /// front of the screen, a non-empty resolution.
    pub fn validate(&self, name: &str) -> Result<(), StageError> {
        let invalid = |field: &'static str, expected: &str| StageError::Invalid {
            path: name.to_owned(),
            field,
            expected: expected.to_owned(),
        };
        let s = &self.screen;
        let finite = self.light.is_finite()
            && s.normal.is_finite()
            && s.center.is_finite()
            && s.up.is_finite()
            && s.offset.is_finite()
            && s.width.is_finite()
            && s.height.is_finite();
        if !finite {
            return Err(invalid("light/screen", "finite numbers"));
        }
        if (s.normal.length() - 1.0).abs() > 1e-3 {
            return Err(invalid("screen.normal", "a unit vector"));
        }
        if (s.normal.dot(s.center) - s.offset).abs() > 1e-3 {
            return Err(invalid("screen.center", "a point on the plane n·x = d"));
        }
        if s.up.cross(s.normal).length() < 1e-3 {
            return Err(invalid(
                "screen.up",
                "a direction not parallel to the normal",
            ));
        }
        if s.width <= 0.0 || s.height <= 0.0 {
            return Err(invalid("screen.width/height", "positive sizes in metres"));
        }
        if s.resolution[0] == 0
            || s.resolution[1] == 0
            || s.resolution[0] > 8192
            || s.resolution[1] > 8192
        {
            return Err(invalid(
                "screen.resolution",
                "two sizes between 1 and 8192 pixels",
            ));
        }
        if s.normal.dot(self.light) - s.offset <= 1e-3 {
            return Err(invalid(
                "light",
                "a position in front of the screen (n·l > d)",
            ));
        }
        let (right, up) = self.screen_axes();
        let lowest = s.center.y - 0.5 * (s.width * right.y.abs() + s.height * up.y.abs());
        if lowest < self.floor_height - 1e-3 {
            return Err(invalid(
                "screen.center/height",
                "a screen rectangle at or above the floor (y ≥ floor_height): below the floor \
                 line shadows fall on the floor, not on the screen",
            ));
        }
        if let Some([near, far]) = self.floor_region {
            let light = s.normal.dot(self.light) - s.offset;
            if !(near.is_finite() && far.is_finite() && 0.0 <= near && near < far && far < light) {
                return Err(invalid(
                    "floor_region",
                    &format!(
                        "[near, far] metres in front of the screen with 0 ≤ near < far < {light} \
                         (the light's distance)"
                    ),
                ));
            }
        }
        for p in &self.props {
            if !(p.center.is_finite()
                && p.half_extents.is_finite()
                && p.half_extents.min_element() > 0.0)
            {
                return Err(invalid("props", "finite centres and positive half extents"));
            }
        }
        Ok(())
    }

    /// Nearest distance in front of the screen an actor stands at when the stage leaves
    /// `floor_region` out.
    pub const DEFAULT_NEAR: f32 = 0.6;
    /// How far from `DEFAULT_NEAR` towards the light actors may stand by default: close to the
    /// light a standing body casts a shadow several times its size.
    pub const DEFAULT_FAR_SHARE: f32 = 0.75;

    /// The floor region `[near, far]` (metres in front of the screen) actors stand in.
    pub fn floor_region(&self) -> [f32; 2] {
        self.floor_region.unwrap_or_else(|| {
            let light = self.screen.normal.dot(self.light) - self.screen.offset;
            let near = Self::DEFAULT_NEAR.min(0.5 * light);
            [near, near + Self::DEFAULT_FAR_SHARE * (light - near)]
        })
    }

    /// In-plane image axes (right, up), orthonormal.
    pub fn screen_axes(&self) -> (Vec3, Vec3) {
        let n = self.screen.normal;
        let up = (self.screen.up - n * n.dot(self.screen.up)).normalize();
        (up.cross(n), up)
    }

    /// Central projection of `p` from the light onto the screen plane, in pixel coordinates
    /// (x right, y down; pixel `(i, j)` covers `[i, i+1] × [j, j+1]`). `None` if `p` is not
    /// strictly between the light's side and the plane's far side (no shadow is cast).
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        let s = &self.screen;
        let ray = p - self.light;
        let denom = s.normal.dot(ray);
        if denom >= -1e-9 {
            return None;
        }
        let t = (s.offset - s.normal.dot(self.light)) / denom;
        if t < 1.0 {
            return None;
        }
        let on_plane = self.light + ray * t;
        let (right, up) = self.screen_axes();
        let local = on_plane - s.center;
        let [w, h] = s.resolution;
        Some(Vec2::new(
            (local.dot(right) / s.width + 0.5) * w as f32,
            (0.5 - local.dot(up) / s.height) * h as f32,
        ))
    }

    /// Image row (y down, may lie outside the image) where the screen meets the floor plane;
    /// `None` for a screen whose "up" has no vertical component.
    pub fn floor_row(&self) -> Option<f32> {
        let (_, up) = self.screen_axes();
        if up.y.abs() < 1e-6 {
            return None;
        }
        let along_up = (self.floor_height - self.screen.center.y) / up.y;
        Some((0.5 - along_up / self.screen.height) * self.screen.resolution[1] as f32)
    }

    /// Metres on the screen per pixel along x and y.
    pub fn pixel_size(&self) -> Vec2 {
        let [w, h] = self.screen.resolution;
        Vec2::new(self.screen.width / w as f32, self.screen.height / h as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_halfway_to_the_screen_casts_at_twice_its_offset() {
        let stage = Stage::default();
        let screen_z = -1.0;
        let halfway_z = (stage.light.z + screen_z) / 2.0;
        let offset = Vec3::new(0.25, 0.1, 0.0);
        let p = Vec3::new(stage.light.x, stage.light.y, halfway_z) + offset;
        let px = stage.project(p).unwrap();
        let pixel = stage.pixel_size();
        let light_foot = stage
            .project(Vec3::new(stage.light.x, stage.light.y, halfway_z))
            .unwrap();
        let shift = (px - light_foot) * pixel;
        assert!(
            (shift.x - 0.5).abs() < 1e-5 && (shift.y + 0.2).abs() < 1e-5,
            "{shift}"
        );
    }

    #[test]
    fn points_behind_the_screen_or_light_cast_nothing() {
        let stage = Stage::default();
        assert!(stage.project(Vec3::new(0.0, 1.0, -2.0)).is_none());
        assert!(stage.project(Vec3::new(0.0, 1.0, 9.0)).is_none());
    }

    #[test]
    fn json_round_trips_and_bad_stages_name_the_field() {
        let stage = Stage::default();
        let text = serde_json::to_string(&stage).unwrap();
        assert_eq!(Stage::parse_json(&text, "s.json").unwrap(), stage);
        let mut bad = stage.clone();
        bad.light.z = -5.0;
        let text = serde_json::to_string(&bad).unwrap();
        let e = Stage::parse_json(&text, "s.json").unwrap_err();
        assert!(e.to_string().starts_with("s.json: light:"), "{e}");
        let e = Stage::parse_json("{\"light\": [0, 1]}", "s.json").unwrap_err();
        assert!(matches!(e, StageError::Syntax { line: 1, .. }), "{e}");
        for region in [[2.0, 1.0], [-0.5, 3.0], [1.0, 8.0], [0.5, f32::NAN]] {
            let mut bad = stage.clone();
            bad.floor_region = Some(region);
            let e = bad.validate("s.json").unwrap_err();
            assert!(e.to_string().starts_with("s.json: floor_region:"), "{e}");
        }
    }

    #[test]
    fn the_floor_region_defaults_towards_the_light_and_can_be_set() {
        let mut stage = Stage::default();
        // The light is 8 m in front of the screen: 0.6 m to 0.6 + 0.75 × 7.4 m.
        let [near, far] = stage.floor_region();
        assert!(
            (near - 0.6).abs() < 1e-6 && (far - 6.15).abs() < 1e-5,
            "{near} {far}"
        );
        stage.floor_region = Some([1.0, 3.0]);
        let text = serde_json::to_string(&stage).unwrap();
        let back = Stage::parse_json(&text, "s.json").unwrap();
        assert_eq!(back.floor_region(), [1.0, 3.0]);
    }
}
