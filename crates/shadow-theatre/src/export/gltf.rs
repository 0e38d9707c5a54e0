//! glTF scene of a solution: the posed skinned bodies (one skinned node per actor, animated over
//! the frames) from [`skeleton::gltf_export::write_glb`], plus the point light
//! (`KHR_lights_punctual`), the screen as a quad and the box props.

use super::{ExportError, ShadowSolution, check_sequence, invalid};
use glam::Vec3;
use serde_json::{Value, json};
use shadow_raster::stage::{BoxProp, Stage};
use skeleton::RigidTransform;
use skeleton::gltf_export::{AnimatedCharacter, write_glb};
use skeleton::mesh::SkinnedMesh;
use std::path::Path;

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const JSON_CHUNK: u32 = 0x4E4F_534A;
const BIN_CHUNK: u32 = 0x004E_4942;

/// Splits a GLB container into its JSON and BIN chunks.
pub(crate) fn split_glb(bytes: &[u8], file: &str) -> Result<(Value, Vec<u8>), ExportError> {
    let word = |at: usize| -> Result<u32, ExportError> {
        bytes
            .get(at..at + 4)
            .and_then(|b| b.try_into().ok())
            .map(u32::from_le_bytes)
            .ok_or_else(|| invalid(file, format!("byte {at}"), "a complete GLB container"))
    };
    if bytes.get(0..4) != Some(b"glTF".as_slice()) || word(4)? != 2 {
        return Err(invalid(file, "header", "GLB version 2"));
    }
    let (mut json, mut bin) = (None, Vec::new());
    let mut at = 12;
    while at + 8 <= bytes.len() {
        let len = word(at)? as usize;
        let kind = word(at + 4)?;
        let data = bytes.get(at + 8..at + 8 + len).ok_or_else(|| {
            invalid(
                file,
                format!("chunk at byte {at}"),
                "a chunk inside the file",
            )
        })?;
        match kind {
            JSON_CHUNK => {
                json = Some(
                    serde_json::from_slice::<Value>(data)
                        .map_err(|e| invalid(file, "JSON chunk", e.to_string()))?,
                )
            }
            BIN_CHUNK => bin = data.to_vec(),
            _ => {}
        }
        at += 8 + len;
    }
    let json = json.ok_or_else(|| invalid(file, "JSON chunk", "a JSON chunk"))?;
    Ok((json, bin))
}

fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let pad = |n: usize| (4 - n % 4) % 4;
    let json_len = json.len() + pad(json.len());
    let bin_len = bin.len() + pad(bin.len());
    let total = 12 + 8 + json_len + 8 + bin_len;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_len as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(json);
    out.extend(std::iter::repeat_n(b' ', pad(json.len())));
    out.extend_from_slice(&(bin_len as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out.extend(std::iter::repeat_n(0u8, pad(bin.len())));
    out
}

/// Appends static triangle meshes to a glTF JSON + BIN pair.
struct Appender<'a> {
    root: &'a mut Value,
    bin: &'a mut Vec<u8>,
}

fn push(root: &mut Value, key: &str, item: Value) -> usize {
    if !root[key].is_array() {
        root[key] = json!([]);
    }
    match root[key].as_array_mut() {
        Some(a) => {
            a.push(item);
            a.len() - 1
        }
        None => 0,
    }
}

impl Appender<'_> {
    fn view(&mut self, bytes: &[u8], target: u32) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        push(
            self.root,
            "bufferViews",
            json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target }),
        )
    }

    fn vec3s(&mut self, v: &[Vec3], bounds: bool) -> usize {
        let bytes: Vec<u8> = v
            .iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let view = self.view(&bytes, ARRAY_BUFFER);
        let mut acc =
            json!({ "bufferView": view, "componentType": FLOAT, "count": v.len(), "type": "VEC3" });
        if bounds {
            let min = v.iter().fold(Vec3::INFINITY, |a, &b| a.min(b));
            let max = v.iter().fold(Vec3::NEG_INFINITY, |a, &b| a.max(b));
            acc["min"] = json!(min.to_array());
            acc["max"] = json!(max.to_array());
        }
        push(self.root, "accessors", acc)
    }

    /// Adds a node with a flat-shaded mesh; returns the node index.
    fn mesh(
        &mut self,
        name: &str,
        positions: &[Vec3],
        normals: &[Vec3],
        indices: &[u32],
        material: usize,
    ) -> usize {
        let position = self.vec3s(positions, true);
        let normal = self.vec3s(normals, false);
        let bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, ELEMENT_ARRAY_BUFFER);
        let idx = push(
            self.root,
            "accessors",
            json!({ "bufferView": view, "componentType": UNSIGNED_INT, "count": indices.len(), "type": "SCALAR" }),
        );
        let mesh = push(
            self.root,
            "meshes",
            json!({ "name": name, "primitives": [{
                "attributes": { "POSITION": position, "NORMAL": normal },
                "indices": idx, "material": material, "mode": 4 }] }),
        );
        push(self.root, "nodes", json!({ "name": name, "mesh": mesh }))
    }
}

/// Corners of the screen rectangle, counter-clockwise seen from the light side.
pub(crate) fn screen_corners(stage: &Stage) -> [Vec3; 4] {
    let s = &stage.screen;
    let up = s.up.normalize_or_zero();
    let right = up.cross(s.normal).normalize_or_zero();
    let (r, u) = (right * (s.width * 0.5), up * (s.height * 0.5));
    [
        s.center - r - u,
        s.center + r - u,
        s.center + r + u,
        s.center - r + u,
    ]
}

/// Flat-shaded box of a prop (24 vertices, outward normals).
fn prop_box(p: &BoxProp) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
    let rot = glam::Quat::from_rotation_y(p.yaw_degrees.to_radians());
    let (mut pos, mut nor, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut n = Vec3::ZERO;
            n[axis] = sign;
            let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = pos.len() as u32;
            for (da, db) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let mut c = n;
                c[a] = da;
                c[b] = db;
                pos.push(p.center + rot * (c * p.half_extents));
                nor.push(rot * n);
            }
            // (a, b, axis) is a right-handed cycle, so corners run counter-clockwise about +n;
            // flip for the negative face.
            if sign > 0.0 {
                idx.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            } else {
                idx.extend([base, base + 2, base + 1, base, base + 3, base + 2]);
            }
        }
    }
    (pos, nor, idx)
}

/// Writes the solution sequence as one binary glTF scene (atomically): per actor a skinned
/// body animated over the frames (`frame * frame_time`; world root baked into the root joint),
/// the point light at `stage.light`, the screen quad and the props of frame 0's stage.
pub fn export_gltf(
    path: &Path,
    body: &SkinnedMesh,
    solutions: &[ShadowSolution],
    frame_time: f64,
) -> Result<(), ExportError> {
    let file = path.display().to_string();
    let actors = check_sequence(&file, body, solutions)?;
    let characters = (0..actors)
        .map(|a| {
            Ok(AnimatedCharacter {
                mesh: body.clone(),
                motion: super::solution_motion(body, solutions, a, frame_time)?,
                world_from_root: RigidTransform::IDENTITY,
            })
        })
        .collect::<Result<Vec<_>, ExportError>>()?;
    let mut tmp_name = path.as_os_str().to_owned();
    tmp_name.push(".characters.tmp");
    let tmp = std::path::PathBuf::from(tmp_name);
    write_glb(&tmp, &characters)?;
    let bytes = std::fs::read(&tmp).map_err(|source| ExportError::Read {
        file: tmp.display().to_string(),
        source,
    });
    let _ = std::fs::remove_file(&tmp);
    let (mut root, mut bin) = split_glb(&bytes?, &file)?;

    let stage = &solutions[0].stage;
    let screen_material = push(
        &mut root,
        "materials",
        json!({ "name": "screen", "doubleSided": true,
                "pbrMetallicRoughness": { "baseColorFactor": [0.95, 0.95, 0.92, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.9 } }),
    );
    let prop_material = push(
        &mut root,
        "materials",
        json!({ "name": "prop",
                "pbrMetallicRoughness": { "baseColorFactor": [0.45, 0.4, 0.35, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.8 } }),
    );
    let mut new_nodes = Vec::new();
    {
        let mut app = Appender {
            root: &mut root,
            bin: &mut bin,
        };
        let corners = screen_corners(stage);
        let normal = stage.screen.normal.normalize_or_zero();
        new_nodes.push(app.mesh(
            "screen",
            &corners,
            &[normal; 4],
            &[0, 1, 2, 0, 2, 3],
            screen_material,
        ));
        for (k, p) in stage.props.iter().enumerate() {
            let (pos, nor, idx) = prop_box(p);
            new_nodes.push(app.mesh(&format!("prop{k}"), &pos, &nor, &idx, prop_material));
        }
    }
    root["extensionsUsed"] = json!(["KHR_lights_punctual"]);
    root["extensions"] = json!({ "KHR_lights_punctual": { "lights": [
        { "name": "stage light", "type": "point", "color": [1.0, 1.0, 1.0], "intensity": 200.0 }
    ] } });
    new_nodes.push(push(
        &mut root,
        "nodes",
        json!({ "name": "light", "translation": stage.light.to_array(),
                "extensions": { "KHR_lights_punctual": { "light": 0 } } }),
    ));
    for n in new_nodes {
        if let Some(nodes) = root["scenes"][0]["nodes"].as_array_mut() {
            nodes.push(json!(n));
        }
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    root["buffers"] = json!([{ "byteLength": bin.len() }]);
    root["asset"]["generator"] = json!("choreo shadow-theatre::export");
    let text = serde_json::to_vec(&root).map_err(|e| invalid(&file, "JSON", e.to_string()))?;
    skeleton::atomic::write_atomic(path, &glb(&text, &bin))
        .map_err(|source| ExportError::Write { file, source })
}
