//! Handle keyframes: where the handles sit on the rest shape and where they go over time.
//! The JSON schema is documented on [`super`].

use super::MorphError;
use glam::DVec2;
use serde_json::Value;
use std::path::Path;

/// How handle positions move between keyframes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Interpolation {
    /// Piecewise linear.
    Linear,
    /// Cubic Hermite with Catmull–Rom tangents (finite differences over time), zero tangents
    /// at the first and last keyframe.
    Smooth,
}

/// A handle: a named point on the rest shape, pixel coordinates (x right, y down).
#[derive(Clone, Debug, PartialEq)]
pub struct Handle {
    pub name: String,
    pub rest: DVec2,
}

/// Handle targets at one time (seconds). `positions[k]` belongs to `handles[k]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframe {
    pub time: f64,
    pub positions: Vec<DVec2>,
}

/// A parsed, validated handle keyframes file.
#[derive(Clone, Debug, PartialEq)]
pub struct HandleKeyframes {
    pub frames: usize,
    pub fps: f64,
    pub interpolation: Interpolation,
    pub handles: Vec<Handle>,
    /// Sorted by strictly increasing time.
    pub keyframes: Vec<Keyframe>,
}

impl HandleKeyframes {
    pub fn read(path: &Path) -> Result<Self, MorphError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| MorphError::Io {
            path: file.clone(),
            message: e.to_string(),
        })?;
        Self::parse(&text).map_err(|e| match e {
            MorphError::Keyframes {
                path: _,
                place,
                message,
            } => MorphError::Keyframes {
                path: file,
                place,
                message,
            },
            other => other,
        })
    }

    /// Parses the JSON text; errors name the JSON path of the offending entry.
    pub fn parse(text: &str) -> Result<Self, MorphError> {
        let root: Value = serde_json::from_str(text).map_err(|e| MorphError::Keyframes {
            path: String::new(),
            place: format!("line {} column {}", e.line(), e.column()),
            message: e.to_string(),
        })?;
        let err = |place: &str, message: String| MorphError::Keyframes {
            path: String::new(),
            place: place.to_string(),
            message,
        };
        let object = root
            .as_object()
            .ok_or_else(|| err("$", "expected an object".into()))?;
        for key in object.keys() {
            if ![
                "frames",
                "fps",
                "interpolation",
                "handles",
                "keyframes",
                "comment",
            ]
            .contains(&key.as_str())
            {
                return Err(err(
                    &format!("$.{key}"),
                    "unknown key (expected frames, fps, interpolation, handles, keyframes, comment)".into(),
                ));
            }
        }
        let frames = match object.get("frames") {
            Some(v) => v
                .as_u64()
                .filter(|&f| (1..=10_000).contains(&f))
                .ok_or_else(|| {
                    err(
                        "$.frames",
                        format!("expected an integer 1–10000, found {v}"),
                    )
                })? as usize,
            None => return Err(err("$.frames", "missing".into())),
        };
        let fps = match object.get("fps") {
            Some(v) => v
                .as_f64()
                .filter(|f| f.is_finite() && *f > 0.0)
                .ok_or_else(|| err("$.fps", format!("expected a positive number, found {v}")))?,
            None => 12.0,
        };
        let interpolation = match object.get("interpolation") {
            None => Interpolation::Smooth,
            Some(v) => match v.as_str() {
                Some("linear") => Interpolation::Linear,
                Some("smooth") => Interpolation::Smooth,
                _ => {
                    return Err(err(
                        "$.interpolation",
                        format!("expected \"linear\" or \"smooth\", found {v}"),
                    ));
                }
            },
        };
        let handle_values = object
            .get("handles")
            .and_then(Value::as_array)
            .ok_or_else(|| err("$.handles", "expected an array of {name, at}".into()))?;
        let mut handles: Vec<Handle> = Vec::with_capacity(handle_values.len());
        for (k, h) in handle_values.iter().enumerate() {
            let place = format!("$.handles[{k}]");
            let name = h
                .get("name")
                .and_then(Value::as_str)
                .ok_or_else(|| err(&format!("{place}.name"), "expected a string".into()))?;
            if name.is_empty() {
                return Err(err(&format!("{place}.name"), "empty name".into()));
            }
            if handles.iter().any(|o| o.name == name) {
                return Err(err(
                    &format!("{place}.name"),
                    format!("duplicate handle name \"{name}\""),
                ));
            }
            let rest = point(h.get("at"), &format!("{place}.at (\"{name}\")"))
                .map_err(|m| err(&format!("{place}.at"), m))?;
            handles.push(Handle {
                name: name.to_string(),
                rest,
            });
        }
        if handles.len() < 2 {
            return Err(err(
                "$.handles",
                format!(
                    "expected at least two handles (ARAP anchors), found {}",
                    handles.len()
                ),
            ));
        }
        let key_values = object
            .get("keyframes")
            .and_then(Value::as_array)
            .ok_or_else(|| err("$.keyframes", "expected an array of {time, handles}".into()))?;
        if key_values.is_empty() {
            return Err(err("$.keyframes", "expected at least one keyframe".into()));
        }
        let mut keyframes: Vec<Keyframe> = Vec::with_capacity(key_values.len());
        for (k, kf) in key_values.iter().enumerate() {
            let place = format!("$.keyframes[{k}]");
            let time = kf
                .get("time")
                .and_then(Value::as_f64)
                .filter(|t| t.is_finite() && *t >= 0.0)
                .ok_or_else(|| {
                    err(
                        &format!("{place}.time"),
                        "expected a number ≥ 0 (seconds)".into(),
                    )
                })?;
            if let Some(prev) = keyframes.last()
                && time <= prev.time
            {
                return Err(err(
                    &format!("{place}.time"),
                    format!("times must increase: {time} after {}", prev.time),
                ));
            }
            let mut positions: Vec<DVec2> = handles.iter().map(|h| h.rest).collect();
            if let Some(moves) = kf.get("handles") {
                let moves = moves.as_object().ok_or_else(|| {
                    err(
                        &format!("{place}.handles"),
                        "expected an object {name: [x, y]}".into(),
                    )
                })?;
                for (name, value) in moves {
                    let slot = handles
                        .iter()
                        .position(|h| &h.name == name)
                        .ok_or_else(|| {
                            err(
                                &format!("{place}.handles.{name}"),
                                format!("no handle named \"{name}\" in $.handles"),
                            )
                        })?;
                    positions[slot] = point(Some(value), name)
                        .map_err(|m| err(&format!("{place}.handles.{name}"), m))?;
                }
            }
            for key in kf.as_object().into_iter().flat_map(|o| o.keys()) {
                if key != "time" && key != "handles" {
                    return Err(err(
                        &format!("{place}.{key}"),
                        "unknown key (expected time, handles)".into(),
                    ));
                }
            }
            keyframes.push(Keyframe { time, positions });
        }
        Ok(Self {
            frames,
            fps,
            interpolation,
            handles,
            keyframes,
        })
    }

    /// Time of frame `i`, seconds.
    pub fn frame_time(&self, i: usize) -> f64 {
        i as f64 / self.fps
    }

    /// Handle positions at time `t` (held constant before the first and after the last key).
    pub fn positions_at(&self, t: f64) -> Vec<DVec2> {
        let keys = &self.keyframes;
        let Some(first) = keys.first() else {
            return self.handles.iter().map(|h| h.rest).collect();
        };
        let last = &keys[keys.len() - 1];
        if t <= first.time {
            return first.positions.clone();
        }
        if t >= last.time {
            return last.positions.clone();
        }
        let seg = keys.windows(2).position(|w| t < w[1].time).unwrap_or(0);
        let (k0, k1) = (&keys[seg], &keys[seg + 1]);
        let dt = k1.time - k0.time;
        let s = (t - k0.time) / dt;
        // Position of handle h at key k (its rest position where a key lacks it).
        let at = |k: usize, h: usize| -> DVec2 {
            keys.get(k)
                .and_then(|kf| kf.positions.get(h))
                .or(self.handles.get(h).map(|handle| &handle.rest))
                .copied()
                .unwrap_or_default()
        };
        match self.interpolation {
            Interpolation::Linear => (0..self.handles.len())
                .map(|h| at(seg, h).lerp(at(seg + 1, h), s))
                .collect(),
            Interpolation::Smooth => {
                let tangent = |k: usize, h: usize| -> DVec2 {
                    if k == 0 || k + 1 == keys.len() {
                        return DVec2::ZERO;
                    }
                    (at(k + 1, h) - at(k - 1, h)) / (keys[k + 1].time - keys[k - 1].time)
                };
                let (h00, h10, h01, h11) = (
                    2.0 * s * s * s - 3.0 * s * s + 1.0,
                    s * s * s - 2.0 * s * s + s,
                    -2.0 * s * s * s + 3.0 * s * s,
                    s * s * s - s * s,
                );
                (0..self.handles.len())
                    .map(|h| {
                        at(seg, h) * h00
                            + tangent(seg, h) * (h10 * dt)
                            + at(seg + 1, h) * h01
                            + tangent(seg + 1, h) * (h11 * dt)
                    })
                    .collect()
            }
        }
    }
}

fn point(value: Option<&Value>, what: &str) -> Result<DVec2, String> {
    let array = value
        .and_then(Value::as_array)
        .ok_or_else(|| format!("{what}: expected [x, y] in pixels"))?;
    match array.as_slice() {
        [x, y] => match (x.as_f64(), y.as_f64()) {
            (Some(x), Some(y)) if x.is_finite() && y.is_finite() => Ok(DVec2::new(x, y)),
            _ => Err(format!(
                "{what}: expected two finite numbers, found {}",
                Value::Array(array.clone())
            )),
        },
        _ => Err(format!(
            "{what}: expected [x, y], found {} numbers",
            array.len()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"{
        "frames": 5, "fps": 4, "interpolation": "linear",
        "handles": [{"name": "a", "at": [0, 0]}, {"name": "b", "at": [10, 0]}],
        "keyframes": [
            {"time": 0},
            {"time": 1, "handles": {"b": [10, 8]}}
        ]
    }"#;

    #[test]
    fn linear_keyframes_interpolate_and_hold() {
        let k = HandleKeyframes::parse(GOOD).unwrap();
        assert_eq!(k.frames, 5);
        assert_eq!(k.frame_time(2), 0.5);
        let mid = k.positions_at(0.5);
        assert_eq!(mid, vec![DVec2::ZERO, DVec2::new(10.0, 4.0)]);
        assert_eq!(k.positions_at(3.0)[1], DVec2::new(10.0, 8.0));
        assert_eq!(k.positions_at(-1.0)[1], DVec2::new(10.0, 0.0));
    }

    #[test]
    fn smooth_keyframes_pass_through_keys_and_ease() {
        let text = GOOD.replace("\"linear\"", "\"smooth\"");
        let k = HandleKeyframes::parse(&text).unwrap();
        assert_eq!(k.positions_at(1.0)[1], DVec2::new(10.0, 8.0));
        // Two keys, zero end tangents: smoothstep, 8 · (3·0.25² − 2·0.25³) = 1.25 at s = 1/4.
        assert!((k.positions_at(0.25)[1].y - 1.25).abs() < 1e-12);
    }

    #[test]
    fn malformed_entries_are_named() {
        let cases = [
            (
                GOOD.replace("\"b\": [10, 8]", "\"c\": [10, 8]"),
                "$.keyframes[1].handles.c",
            ),
            (
                GOOD.replace("\"time\": 1", "\"time\": 0"),
                "$.keyframes[1].time",
            ),
            (GOOD.replace("[10, 0]", "[10]"), "$.handles[1].at"),
            (
                GOOD.replace("\"name\": \"b\"", "\"name\": \"a\""),
                "$.handles[1].name",
            ),
            (GOOD.replace("\"linear\"", "\"cubic\""), "$.interpolation"),
            (GOOD.replace("\"frames\": 5", "\"frames\": 0"), "$.frames"),
            (
                GOOD.replace("[10, 8]", "[10, \"x\"]"),
                "$.keyframes[1].handles.b",
            ),
        ];
        for (text, place) in cases {
            let message = HandleKeyframes::parse(&text).unwrap_err().to_string();
            assert!(message.contains(place), "{place}: {message}");
        }
        let syntax = HandleKeyframes::parse("{\"frames\": 3,,}")
            .unwrap_err()
            .to_string();
        assert!(syntax.contains("line 1 column"), "{syntax}");
    }
}
