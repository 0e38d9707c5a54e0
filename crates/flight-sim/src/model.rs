//! Creature models: a tree of rigid bodies connected by joints, with mass properties from
//! boxes/capsules, thin-shell wing polygons, joint limits, damping, passive springs and PD gains.
//! Loaded from the JSON schema documented in `assets/creatures/README.md`.

use crate::spatial::spatial_inertia;
use nalgebra::{Matrix3, Matrix6, Vector3};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;

/// Errors while reading or validating a creature file.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: JSON error at line {line}, column {column}: {message}")]
    Json {
        file: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{file}: bodies[{index}] ({body}): {message}")]
    Body {
        file: String,
        index: usize,
        body: String,
        message: String,
    },
    #[error("{file}: {message}")]
    Creature { file: String, message: String },
}

/// How a body is connected to its parent (or to the world for a root).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// Six-DoF floating base: position and unit quaternion; velocity is the body-frame spatial
    /// velocity (angular, linear).
    Free,
    /// Rigidly welded to the parent.
    Fixed,
    /// One angle about `axis` (unit, parent = child frame at zero angle).
    Revolute { axis: Vector3<f64> },
    /// Two angles: rotation about `axes[0]` then about `axes[1]` (parent_from_child = R0·R1).
    Universal { axes: [Vector3<f64>; 2] },
    /// Three rotational DoF stored as a unit quaternion (parent_from_child); velocity is the
    /// relative angular velocity in the child frame.
    Ball,
}

impl JointKind {
    /// Number of position coordinates.
    pub fn nq(&self) -> usize {
        match self {
            JointKind::Free => 7,
            JointKind::Fixed => 0,
            JointKind::Revolute { .. } => 1,
            JointKind::Universal { .. } => 2,
            JointKind::Ball => 4,
        }
    }
    /// Number of velocity coordinates (degrees of freedom).
    pub fn nv(&self) -> usize {
        match self {
            JointKind::Free => 6,
            JointKind::Fixed => 0,
            JointKind::Revolute { .. } => 1,
            JointKind::Universal { .. } => 2,
            JointKind::Ball => 3,
        }
    }
    /// Short type name as used in the JSON schema.
    pub fn name(&self) -> &'static str {
        match self {
            JointKind::Free => "free",
            JointKind::Fixed => "fixed",
            JointKind::Revolute { .. } => "revolute",
            JointKind::Universal { .. } => "universal",
            JointKind::Ball => "ball",
        }
    }
}

/// Joint parameters: limits (angles, revolute/universal only), passive spring-damper and servo.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub kind: JointKind,
    /// Lower / upper angle limits per DoF (radians); `None` when unlimited.
    pub limits: Option<([f64; 3], [f64; 3])>,
    /// Viscous damping torque −d·q̇ per DoF.
    pub damping: f64,
    /// Passive spring torque −k·(q − rest) (rotation vector for ball joints).
    pub stiffness: f64,
    /// Spring rest angles per DoF.
    pub rest: [f64; 3],
    /// Whether a PD servo drives this joint.
    pub actuated: bool,
    /// Proportional gain (N·m/rad).
    pub kp: f64,
    /// Derivative gain (N·m·s/rad).
    pub kd: f64,
    /// Servo torque limit per DoF (N·m); `f64::INFINITY` when not limited.
    pub torque_limit: f64,
}

/// Collision / inertia primitive in the body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Full side lengths of a box centred at the body's centre of mass.
    Box { size: Vector3<f64> },
    /// Capsule along a body axis (0 = x, 1 = y, 2 = z); `length` excludes the caps.
    Capsule {
        radius: f64,
        length: f64,
        axis: usize,
    },
}

impl Shape {
    /// Volume in m³.
    pub fn volume(&self) -> f64 {
        match *self {
            Shape::Box { size } => size.x * size.y * size.z,
            Shape::Capsule { radius, length, .. } => {
                std::f64::consts::PI * radius * radius * (length + 4.0 / 3.0 * radius)
            }
        }
    }

    /// Rotational inertia about the centre for a solid of uniform density and mass `m`.
    pub fn inertia(&self, m: f64) -> Matrix3<f64> {
        match *self {
            Shape::Box { size } => {
                let (x2, y2, z2) = (size.x * size.x, size.y * size.y, size.z * size.z);
                Matrix3::from_diagonal(&Vector3::new(
                    m * (y2 + z2) / 12.0,
                    m * (x2 + z2) / 12.0,
                    m * (x2 + y2) / 12.0,
                ))
            }
            Shape::Capsule {
                radius: r,
                length: l,
                axis,
            } => {
                // Cylinder plus two hemispheres, mass split by volume.
                let vc = std::f64::consts::PI * r * r * l;
                let vs = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
                let (mc, ms) = (m * vc / (vc + vs), m * vs / (vc + vs));
                let axial = mc * r * r / 2.0 + ms * 2.0 * r * r / 5.0;
                let hemi_offset = l / 2.0 + 3.0 * r / 8.0;
                let trans = mc * (l * l / 12.0 + r * r / 4.0)
                    + ms * (2.0 * r * r / 5.0 + hemi_offset * hemi_offset
                        - (3.0 * r / 8.0) * (3.0 * r / 8.0));
                let mut d = Vector3::repeat(trans);
                d[axis] = axial;
                Matrix3::from_diagonal(&d)
            }
        }
    }

    /// Half extents of the bounding box.
    pub fn half_extents(&self) -> Vector3<f64> {
        match *self {
            Shape::Box { size } => size / 2.0,
            Shape::Capsule {
                radius,
                length,
                axis,
            } => {
                let mut h = Vector3::repeat(radius);
                h[axis] += length / 2.0;
                h
            }
        }
    }
}

/// A planar thin-shell polygon (wing or tail membrane) in the body frame (§5.3.1).
#[derive(Debug, Clone, PartialEq)]
pub struct Shell {
    pub name: String,
    pub vertices: Vec<Vector3<f64>>,
    /// Area-weighted centroid (body frame).
    pub centroid: Vector3<f64>,
    /// Unit normal (body frame), right-handed from the vertex order.
    pub normal: Vector3<f64>,
    /// Area in m².
    pub area: f64,
}

impl Shell {
    /// Builds a shell from its vertices (at least three, non-degenerate).
    pub fn new(name: String, vertices: Vec<Vector3<f64>>) -> Option<Shell> {
        if vertices.len() < 3 {
            return None;
        }
        let o = vertices[0];
        let mut area_vec = Vector3::zeros();
        let mut centroid = Vector3::zeros();
        for w in 1..vertices.len() - 1 {
            let cross = (vertices[w] - o).cross(&(vertices[w + 1] - o));
            let tri_centroid = (o + vertices[w] + vertices[w + 1]) / 3.0;
            let a = cross.norm() / 2.0;
            area_vec += cross / 2.0;
            centroid += tri_centroid * a;
        }
        let area = area_vec.norm();
        if !(area > 1e-12) {
            return None;
        }
        let tri_area_sum: f64 = (1..vertices.len() - 1)
            .map(|w| (vertices[w] - o).cross(&(vertices[w + 1] - o)).norm() / 2.0)
            .sum();
        Some(Shell {
            name,
            centroid: centroid / tri_area_sum,
            normal: area_vec / area,
            area,
            vertices,
        })
    }
}

/// One rigid body of the tree with its joint to the parent.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    pub name: String,
    /// Parent body index (always smaller than this body's index); `None` = the world.
    pub parent: Option<usize>,
    pub joint: Joint,
    /// Joint origin in the parent frame (in the world frame for a root). The body frame sits at
    /// the joint and is parallel to the parent frame at zero joint angles.
    pub parent_from_joint: Vector3<f64>,
    pub mass: f64,
    /// Centre of mass in the body frame.
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass (body axes).
    pub inertia_com: Matrix3<f64>,
    /// 6×6 spatial inertia at the body origin (angular; linear ordering).
    pub spatial_inertia: Matrix6<f64>,
    pub shape: Option<Shape>,
    pub shells: Vec<Shell>,
    /// First index of this joint in the position vector q.
    pub q_index: usize,
    /// First index of this joint in the velocity vector v.
    pub v_index: usize,
}

/// The default surroundings of a creature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Habitat {
    Air,
    Water,
    Ground,
}

/// A creature: bodies in topological order (parents before children).
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    pub habitat: Habitat,
    pub bodies: Vec<Body>,
    pub nq: usize,
    pub nv: usize,
}

impl Model {
    /// Total mass.
    pub fn mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.mass).sum()
    }
    /// Number of servo-actuated DoF.
    pub fn actuated_dof(&self) -> usize {
        self.bodies
            .iter()
            .filter(|b| b.joint.actuated)
            .map(|b| b.joint.kind.nv())
            .sum()
    }
    /// Index of the body called `name`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }
    /// Builds a model from bodies given in any order, checking names, parents and cycles.
    pub fn from_spec(spec: CreatureSpec, file: &str) -> Result<Model, ModelError> {
        build(spec, file)
    }
    /// Reads and validates a creature JSON file.
    pub fn load(path: &Path) -> Result<Model, ModelError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            file: file.clone(),
            source,
        })?;
        Model::from_json(&text, &file)
    }
    /// Parses and validates creature JSON text; `file` names the source in errors.
    pub fn from_json(text: &str, file: &str) -> Result<Model, ModelError> {
        let spec: CreatureSpec = serde_json::from_str(text).map_err(|e| ModelError::Json {
            file: file.to_string(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        build(spec, file)
    }
}

/// JSON schema: the whole creature.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CreatureSpec {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub bodies: Vec<BodySpec>,
    /// Where the creature lives: "air" (default), "water" (zero gravity, as in the thesis) or
    /// "ground" (air with a ground plane at y = 0).
    #[serde(default)]
    pub environment: Option<String>,
}

/// JSON schema: one body.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    pub name: String,
    #[serde(default)]
    pub parent: Option<String>,
    pub joint: JointSpec,
    /// Joint position in the parent frame (world frame for the root).
    #[serde(default)]
    pub offset: [f64; 3],
    pub mass: f64,
    /// Centre of the shape (= centre of mass) relative to the joint, body frame.
    #[serde(default)]
    pub com: [f64; 3],
    #[serde(default)]
    pub shape: Option<ShapeSpec>,
    /// Explicit diagonal inertia about the centre of mass (overrides the shape's).
    #[serde(default)]
    pub inertia: Option<[f64; 3]>,
    #[serde(default)]
    pub shells: Vec<ShellSpec>,
}

/// JSON schema: a joint.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    #[serde(rename = "type")]
    pub kind: String,
    #[serde(default)]
    pub axis: Option<[f64; 3]>,
    #[serde(default)]
    pub axes: Option<[[f64; 3]; 2]>,
    #[serde(default)]
    pub lower: Option<Vec<f64>>,
    #[serde(default)]
    pub upper: Option<Vec<f64>>,
    #[serde(default)]
    pub damping: f64,
    #[serde(default)]
    pub stiffness: f64,
    #[serde(default)]
    pub rest: Option<Vec<f64>>,
    #[serde(default)]
    pub actuated: Option<bool>,
    #[serde(default)]
    pub kp: f64,
    #[serde(default)]
    pub kd: Option<f64>,
    #[serde(default)]
    pub torque_limit: Option<f64>,
}

/// JSON schema: `{"box": [sx, sy, sz]}` or `{"capsule": {"radius", "length", "axis"}}`.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum ShapeSpec {
    Box([f64; 3]),
    Capsule {
        radius: f64,
        length: f64,
        axis: String,
    },
}

/// JSON schema: a thin-shell polygon.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShellSpec {
    #[serde(default)]
    pub name: String,
    pub vertices: Vec<[f64; 3]>,
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn build(spec: CreatureSpec, file: &str) -> Result<Model, ModelError> {
    let berr = |index: usize, body: &str, message: String| ModelError::Body {
        file: file.to_string(),
        index,
        body: body.to_string(),
        message,
    };
    if spec.bodies.is_empty() {
        return Err(ModelError::Creature {
            file: file.to_string(),
            message: "`bodies` is empty: expected at least one body".into(),
        });
    }
    let mut by_name: HashMap<&str, usize> = HashMap::new();
    for (i, b) in spec.bodies.iter().enumerate() {
        if let Some(prev) = by_name.insert(b.name.as_str(), i) {
            return Err(berr(
                i,
                &b.name,
                format!("duplicate body name (also bodies[{prev}])"),
            ));
        }
    }
    // Parent indices and cycle detection.
    let mut parent_of: Vec<Option<usize>> = Vec::with_capacity(spec.bodies.len());
    for (i, b) in spec.bodies.iter().enumerate() {
        match &b.parent {
            None => parent_of.push(None),
            Some(p) => match by_name.get(p.as_str()) {
                Some(&pi) if pi == i => {
                    return Err(berr(i, &b.name, "body is its own parent".into()));
                }
                Some(&pi) => parent_of.push(Some(pi)),
                None => {
                    return Err(berr(
                        i,
                        &b.name,
                        format!("parent `{p}` is not a body of this creature"),
                    ));
                }
            },
        }
    }
    for start in 0..spec.bodies.len() {
        let mut cur = start;
        let mut steps = 0;
        while let Some(p) = parent_of[cur] {
            cur = p;
            steps += 1;
            if steps > spec.bodies.len() {
                return Err(berr(
                    start,
                    &spec.bodies[start].name,
                    "parent chain has a cycle: the bodies must form a tree".into(),
                ));
            }
        }
    }
    // Topological order: depth-first from roots, keeping file order among siblings.
    let mut order = Vec::with_capacity(spec.bodies.len());
    let mut stack: Vec<usize> = (0..spec.bodies.len())
        .rev()
        .filter(|&i| parent_of[i].is_none())
        .collect();
    while let Some(i) = stack.pop() {
        order.push(i);
        for c in (0..spec.bodies.len()).rev() {
            if parent_of[c] == Some(i) {
                stack.push(c);
            }
        }
    }
    let mut new_index = vec![0usize; spec.bodies.len()];
    for (k, &i) in order.iter().enumerate() {
        new_index[i] = k;
    }

    let mut bodies = Vec::with_capacity(order.len());
    let (mut nq, mut nv) = (0usize, 0usize);
    for &i in &order {
        let b = &spec.bodies[i];
        let e = |m: String| berr(i, &b.name, m);
        let unit = |a: [f64; 3], what: &str| -> Result<Vector3<f64>, ModelError> {
            let v = v3(a);
            let n = v.norm();
            if !(n > 1e-9) || !n.is_finite() {
                return Err(e(format!("joint.{what} must be a non-zero vector")));
            }
            Ok(v / n)
        };
        let j = &b.joint;
        let kind = match j.kind.as_str() {
            "free" => JointKind::Free,
            "fixed" => JointKind::Fixed,
            "revolute" | "hinge" => JointKind::Revolute {
                axis: unit(
                    j.axis
                        .ok_or_else(|| e("revolute joint needs `axis`".into()))?,
                    "axis",
                )?,
            },
            "universal" => {
                let a = j
                    .axes
                    .ok_or_else(|| e("universal joint needs `axes` (two vectors)".into()))?;
                let (a0, a1) = (unit(a[0], "axes[0]")?, unit(a[1], "axes[1]")?);
                if a0.cross(&a1).norm() < 1e-6 {
                    return Err(e("universal joint axes must not be parallel".into()));
                }
                JointKind::Universal { axes: [a0, a1] }
            }
            "ball" => JointKind::Ball,
            other => {
                return Err(e(format!(
                    "joint.type `{other}`: expected free, fixed, revolute, universal or ball"
                )));
            }
        };
        if kind == JointKind::Free && b.parent.is_some() {
            return Err(e("a free joint is allowed only on a root body".into()));
        }
        let angles = match kind {
            JointKind::Revolute { .. } => 1,
            JointKind::Universal { .. } => 2,
            JointKind::Ball => 3,
            _ => 0,
        };
        let read3 = |v: &Option<Vec<f64>>, what: &str| -> Result<Option<[f64; 3]>, ModelError> {
            match v {
                None => Ok(None),
                Some(list) if list.len() == angles => {
                    let mut out = [0.0; 3];
                    out[..angles].copy_from_slice(list);
                    Ok(Some(out))
                }
                Some(list) => Err(e(format!(
                    "joint.{what} has {} values: expected {angles} for a {} joint",
                    list.len(),
                    kind.name()
                ))),
            }
        };
        let limits = match (read3(&j.lower, "lower")?, read3(&j.upper, "upper")?) {
            (None, None) => None,
            (Some(lo), Some(hi)) => {
                if matches!(kind, JointKind::Ball) {
                    return Err(e(
                        "limits are supported on revolute and universal joints only".into(),
                    ));
                }
                if (0..angles).any(|k| lo[k] > hi[k]) {
                    return Err(e("joint.lower must not exceed joint.upper".into()));
                }
                Some((lo, hi))
            }
            _ => return Err(e("joint needs both `lower` and `upper` or neither".into())),
        };
        let rest = read3(&j.rest, "rest")?.unwrap_or([0.0; 3]);
        let actuated = j.actuated.unwrap_or(j.kp > 0.0) && angles > 0;
        let kd = j.kd.unwrap_or(2.0 * j.kp.max(0.0).sqrt());
        for (v, what) in [
            (j.damping, "damping"),
            (j.stiffness, "stiffness"),
            (j.kp, "kp"),
            (kd, "kd"),
        ] {
            if !(v >= 0.0) || !v.is_finite() {
                return Err(e(format!(
                    "joint.{what} must be a finite number ≥ 0, got {v}"
                )));
            }
        }
        let torque_limit = j.torque_limit.unwrap_or(f64::INFINITY);
        if !(torque_limit > 0.0) {
            return Err(e("joint.torque_limit must be > 0".into()));
        }
        if !(b.mass > 0.0) || !b.mass.is_finite() {
            return Err(e(format!("mass must be > 0, got {}", b.mass)));
        }
        let shape = match &b.shape {
            None => None,
            Some(ShapeSpec::Box(s)) => {
                if s.iter().any(|&x| !(x > 0.0)) {
                    return Err(e("shape.box sizes must be > 0".into()));
                }
                Some(Shape::Box { size: v3(*s) })
            }
            Some(ShapeSpec::Capsule {
                radius,
                length,
                axis,
            }) => {
                let axis = match axis.as_str() {
                    "x" => 0,
                    "y" => 1,
                    "z" => 2,
                    other => {
                        return Err(e(format!(
                            "shape.capsule.axis `{other}`: expected x, y or z"
                        )));
                    }
                };
                if !(*radius > 0.0) || !(*length >= 0.0) {
                    return Err(e("capsule radius must be > 0 and length ≥ 0".into()));
                }
                Some(Shape::Capsule {
                    radius: *radius,
                    length: *length,
                    axis,
                })
            }
        };
        let inertia_com = match (b.inertia, shape) {
            (Some(d), _) => {
                if d.iter().any(|&x| !(x > 0.0)) {
                    return Err(e("inertia values must be > 0".into()));
                }
                Matrix3::from_diagonal(&v3(d))
            }
            (None, Some(s)) => s.inertia(b.mass),
            (None, None) => {
                return Err(e(
                    "needs a `shape` or an `inertia` to define its inertia".into()
                ));
            }
        };
        let com = v3(b.com);
        let mut shells = Vec::with_capacity(b.shells.len());
        for (k, s) in b.shells.iter().enumerate() {
            let name = if s.name.is_empty() {
                format!("{}.shell{k}", b.name)
            } else {
                s.name.clone()
            };
            let verts: Vec<Vector3<f64>> = s.vertices.iter().map(|&a| v3(a)).collect();
            let shell = Shell::new(name, verts).ok_or_else(|| {
                e(format!(
                    "shells[{k}] needs ≥ 3 vertices spanning a non-zero area"
                ))
            })?;
            shells.push(shell);
        }
        let parent = parent_of[i].map(|p| new_index[p]);
        bodies.push(Body {
            name: b.name.clone(),
            parent,
            joint: Joint {
                kind,
                limits,
                damping: j.damping,
                stiffness: j.stiffness,
                rest,
                actuated,
                kp: j.kp,
                kd,
                torque_limit,
            },
            parent_from_joint: v3(b.offset),
            mass: b.mass,
            com,
            inertia_com,
            spatial_inertia: spatial_inertia(b.mass, &com, &inertia_com),
            shape,
            shells,
            q_index: nq,
            v_index: nv,
        });
        nq += kind.nq();
        nv += kind.nv();
    }
    let habitat = match spec.environment.as_deref() {
        None | Some("air") => Habitat::Air,
        Some("water") => Habitat::Water,
        Some("ground") => Habitat::Ground,
        Some(other) => {
            return Err(ModelError::Creature {
                file: file.to_string(),
                message: format!("environment `{other}`: expected air, water or ground"),
            });
        }
    };
    Ok(Model {
        name: spec.name,
        habitat,
        bodies,
        nq,
        nv,
    })
}
