//! Trajectory output: a CSV of generalized coordinates and energy per sample, and a binary glTF
//! (.glb) with one node per body (box and wing-membrane meshes) animated by translation and
//! rotation channels. Files are written atomically.

use crate::model::{JointKind, Model};
use crate::sim::Simulator;
use nalgebra::{UnitQuaternion, Vector3};
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// Errors while writing outputs.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{file}: cannot write: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("nothing to export: the recording has no frames")]
    Empty,
}

/// One recorded sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub time: f64,
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub kinetic: f64,
    pub potential: f64,
    /// world_from_body per body: (translation, rotation).
    pub poses: Vec<(Vector3<f64>, UnitQuaternion<f64>)>,
}

/// A list of samples of one simulation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    pub frames: Vec<Frame>,
}

impl Recording {
    /// Appends the simulator's current state.
    pub fn record(&mut self, sim: &mut Simulator) {
        let e = sim.energy();
        let poses = sim
            .bodies()
            .iter()
            .map(|b| (b.position, UnitQuaternion::from_matrix(&b.world_from_body)))
            .collect();
        self.frames.push(Frame {
            time: sim.state.time,
            q: sim.state.q.as_slice().to_vec(),
            v: sim.state.v.as_slice().to_vec(),
            kinetic: e.kinetic,
            potential: e.potential,
            poses,
        });
    }
}

/// Column names of q and v (`body.x`, `body.qw`, `body.0`, …).
pub fn coordinate_names(model: &Model) -> (Vec<String>, Vec<String>) {
    let mut qn = Vec::with_capacity(model.nq);
    let mut vn = Vec::with_capacity(model.nv);
    for b in &model.bodies {
        let n = &b.name;
        match b.joint.kind {
            JointKind::Free => {
                for s in ["x", "y", "z", "qw", "qx", "qy", "qz"] {
                    qn.push(format!("q.{n}.{s}"));
                }
                for s in ["wx", "wy", "wz", "vx", "vy", "vz"] {
                    vn.push(format!("v.{n}.{s}"));
                }
            }
            JointKind::Ball => {
                for s in ["qw", "qx", "qy", "qz"] {
                    qn.push(format!("q.{n}.{s}"));
                }
                for s in ["wx", "wy", "wz"] {
                    vn.push(format!("v.{n}.{s}"));
                }
            }
            k => {
                for i in 0..k.nv() {
                    qn.push(format!("q.{n}.{i}"));
                    vn.push(format!("v.{n}.{i}"));
                }
            }
        }
    }
    (qn, vn)
}

/// Writes `time, q…, v…, kinetic, potential` per frame.
pub fn write_csv(path: &Path, model: &Model, rec: &Recording) -> Result<(), ExportError> {
    let (qn, vn) = coordinate_names(model);
    let mut out = String::new();
    out.push_str("time");
    for n in qn.iter().chain(&vn) {
        out.push(',');
        out.push_str(n);
    }
    out.push_str(",kinetic,potential\n");
    for f in &rec.frames {
        let _ = write!(out, "{}", f.time);
        for x in f.q.iter().chain(&f.v) {
            let _ = write!(out, ",{x}");
        }
        let _ = writeln!(out, ",{},{}", f.kinetic, f.potential);
    }
    skeleton::atomic::write_atomic(path, out.as_bytes()).map_err(|source| ExportError::Io {
        file: path.display().to_string(),
        source,
    })
}

struct Bin {
    data: Vec<u8>,
    views: Vec<serde_json::Value>,
    accessors: Vec<serde_json::Value>,
}

impl Bin {
    fn push(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
        let mut view =
            json!({"buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.data.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }
    fn floats(
        &mut self,
        v: &[f32],
        kind: &str,
        comps: usize,
        target: Option<u32>,
        minmax: bool,
    ) -> usize {
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.push(&bytes, target);
        let mut acc = json!({"bufferView": view, "componentType": 5126, "count": v.len() / comps, "type": kind});
        if minmax {
            let mut lo = vec![f32::INFINITY; comps];
            let mut hi = vec![f32::NEG_INFINITY; comps];
            for c in v.chunks(comps) {
                for k in 0..comps {
                    lo[k] = lo[k].min(c[k]);
                    hi[k] = hi[k].max(c[k]);
                }
            }
            acc["min"] = json!(lo);
            acc["max"] = json!(hi);
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }
    fn indices(&mut self, v: &[u32]) -> usize {
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.push(&bytes, Some(34963));
        self.accessors.push(
            json!({"bufferView": view, "componentType": 5125, "count": v.len(), "type": "SCALAR"}),
        );
        self.accessors.len() - 1
    }
}

/// Writes an animated binary glTF of the recording: one node per body (world transforms).
pub fn write_glb(path: &Path, model: &Model, rec: &Recording) -> Result<(), ExportError> {
    if rec.frames.is_empty() {
        return Err(ExportError::Empty);
    }
    let mut bin = Bin {
        data: Vec::new(),
        views: Vec::new(),
        accessors: Vec::new(),
    };
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    for b in &model.bodies {
        let mut prims = Vec::new();
        if let Some(shape) = &b.shape {
            let h = shape.half_extents();
            let mut pos = Vec::with_capacity(24);
            for k in 0..8u32 {
                let s = |bit: u32| if k & bit == 0 { -1.0 } else { 1.0 };
                let p = b.com + Vector3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z);
                pos.extend([p.x as f32, p.y as f32, p.z as f32]);
            }
            // Corner k has bits (x, y, z); faces wound outwards.
            let faces: [[u32; 4]; 6] = [
                [0, 4, 6, 2],
                [1, 3, 7, 5],
                [0, 1, 5, 4],
                [2, 6, 7, 3],
                [0, 2, 3, 1],
                [4, 5, 7, 6],
            ];
            let idx: Vec<u32> = faces
                .iter()
                .flat_map(|f| [f[0], f[1], f[2], f[0], f[2], f[3]])
                .collect();
            let pa = bin.floats(&pos, "VEC3", 3, Some(34962), true);
            let ia = bin.indices(&idx);
            prims.push(json!({"attributes": {"POSITION": pa}, "indices": ia, "material": 0}));
        }
        if !b.shells.is_empty() {
            let mut pos = Vec::new();
            let mut idx = Vec::new();
            for s in &b.shells {
                let base = (pos.len() / 3) as u32;
                for v in &s.vertices {
                    pos.extend([v.x as f32, v.y as f32, v.z as f32]);
                }
                for w in 1..s.vertices.len() as u32 - 1 {
                    idx.extend([base, base + w, base + w + 1]);
                }
            }
            let pa = bin.floats(&pos, "VEC3", 3, Some(34962), true);
            let ia = bin.indices(&idx);
            prims.push(json!({"attributes": {"POSITION": pa}, "indices": ia, "material": 1}));
        }
        let mut node = json!({"name": b.name});
        if !prims.is_empty() {
            meshes.push(json!({"name": b.name, "primitives": prims}));
            node["mesh"] = json!(meshes.len() - 1);
        }
        nodes.push(node);
    }
    let times: Vec<f32> = rec.frames.iter().map(|f| f.time as f32).collect();
    let t_acc = bin.floats(&times, "SCALAR", 1, None, true);
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for (i, node) in nodes.iter_mut().enumerate() {
        let mut tr = Vec::with_capacity(times.len() * 3);
        let mut rot = Vec::with_capacity(times.len() * 4);
        for f in &rec.frames {
            let (p, r) = f
                .poses
                .get(i)
                .copied()
                .unwrap_or((Vector3::zeros(), UnitQuaternion::identity()));
            tr.extend([p.x as f32, p.y as f32, p.z as f32]);
            rot.extend([r.i as f32, r.j as f32, r.k as f32, r.w as f32]);
        }
        let a = bin.floats(&tr, "VEC3", 3, None, false);
        samplers.push(json!({"input": t_acc, "output": a, "interpolation": "LINEAR"}));
        channels.push(
            json!({"sampler": samplers.len() - 1, "target": {"node": i, "path": "translation"}}),
        );
        let a = bin.floats(&rot, "VEC4", 4, None, false);
        samplers.push(json!({"input": t_acc, "output": a, "interpolation": "LINEAR"}));
        channels.push(
            json!({"sampler": samplers.len() - 1, "target": {"node": i, "path": "rotation"}}),
        );
        if let Some((p, r)) = rec.frames[0].poses.get(i) {
            node["translation"] = json!([p.x as f32, p.y as f32, p.z as f32]);
            node["rotation"] = json!([r.i as f32, r.j as f32, r.k as f32, r.w as f32]);
        }
    }
    while !bin.data.len().is_multiple_of(4) {
        bin.data.push(0);
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": "choreo flight-sim"},
        "scene": 0,
        "scenes": [{"name": model.name, "nodes": (0..model.bodies.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": [
            {"name": "body", "pbrMetallicRoughness": {"baseColorFactor": [0.55, 0.45, 0.35, 1.0], "metallicFactor": 0.0}},
            {"name": "membrane", "doubleSided": true, "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.3, 0.25, 1.0], "metallicFactor": 0.0}}
        ],
        "animations": [{"name": "simulation", "samplers": samplers, "channels": channels}],
        "buffers": [{"byteLength": bin.data.len()}],
        "bufferViews": bin.views,
        "accessors": bin.accessors,
    });
    let mut text = doc.to_string().into_bytes();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + bin.data.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.data.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin.data);
    skeleton::atomic::write_atomic(path, &out).map_err(|source| ExportError::Io {
        file: path.display().to_string(),
        source,
    })
}
