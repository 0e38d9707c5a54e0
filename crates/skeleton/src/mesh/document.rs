//! From bytes to a checked glTF document: GLB container, JSON, index validation, the default
//! scene, an acyclic node forest and loaded buffers.

use super::GltfError;
use std::path::Path;

/// A parsed, validated document with its buffers and each node's parent.
pub(crate) struct Loaded {
    pub document: gltf::Document,
    pub buffers: Vec<gltf::buffer::Data>,
    pub parent: Vec<Option<usize>>,
}

const GLB_MAGIC: &[u8; 4] = b"glTF";
const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

/// Splits a GLB container into its JSON and optional BIN chunk.
fn split_glb<'a>(file: &str, bytes: &'a [u8]) -> Result<(&'a [u8], Option<&'a [u8]>), GltfError> {
    let err = |message: String| GltfError::Glb {
        file: file.to_string(),
        message,
    };
    if bytes.len() < 12 {
        return Err(err(format!(
            "header truncated: {} bytes, expected at least 12",
            bytes.len()
        )));
    }
    if !bytes.starts_with(GLB_MAGIC) {
        let magic = bytes.get(..4).unwrap_or(&[]);
        return Err(err(format!(
            "magic {:?}, expected \"glTF\"",
            String::from_utf8_lossy(magic)
        )));
    }
    let version = u32_at(bytes, 4).unwrap_or(0);
    if version != 2 {
        return Err(err(format!("version {version}, expected 2")));
    }
    let length = u32_at(bytes, 8).unwrap_or(0) as usize;
    if length > bytes.len() {
        return Err(err(format!(
            "header says {length} bytes but the file has {} (truncated)",
            bytes.len()
        )));
    }
    let body = bytes.get(..length).unwrap_or(&[]);
    let mut chunks = Vec::new();
    let mut at = 12usize;
    while at < body.len() {
        let (Some(chunk_len), Some(kind)) = (u32_at(body, at), u32_at(body, at + 4)) else {
            return Err(err(format!("chunk header at byte {at} truncated")));
        };
        let start = at + 8;
        let end = start
            .checked_add(chunk_len as usize)
            .filter(|&e| e <= body.len())
            .ok_or_else(|| {
                err(format!(
                    "chunk at byte {at} claims {chunk_len} bytes, only {} remain (truncated)",
                    body.len().saturating_sub(start)
                ))
            })?;
        chunks.push((kind, body.get(start..end).unwrap_or(&[])));
        at = end;
    }
    match chunks.first() {
        Some(&(CHUNK_JSON, json)) => {
            let bin = chunks
                .get(1)
                .filter(|(kind, _)| *kind == CHUNK_BIN)
                .map(|&(_, b)| b);
            Ok((json, bin))
        }
        Some(&(kind, _)) => Err(err(format!(
            "first chunk has type 0x{kind:08x}, expected JSON (0x{CHUNK_JSON:08x})"
        ))),
        None => Err(err("no JSON chunk".into())),
    }
}

/// Fills in what the gltf crate wrongly requires (`scene.nodes` is optional in glTF 2.0) and
/// rejects what its validator would index unchecked (a POSITION accessor out of range).
fn patch_and_precheck(file: &str, root: &mut serde_json::Value) -> Result<(), GltfError> {
    if let Some(scenes) = root.get_mut("scenes").and_then(|s| s.as_array_mut()) {
        for scene in scenes.iter_mut().filter_map(|s| s.as_object_mut()) {
            scene
                .entry("nodes")
                .or_insert_with(|| serde_json::Value::Array(Vec::new()));
        }
    }
    let accessor_count = root
        .get("accessors")
        .and_then(|a| a.as_array())
        .map_or(0, Vec::len);
    let meshes = root.get("meshes").and_then(|m| m.as_array());
    for (m, mesh) in meshes.into_iter().flatten().enumerate() {
        let primitives = mesh.get("primitives").and_then(|p| p.as_array());
        for (p, primitive) in primitives.into_iter().flatten().enumerate() {
            let position = primitive.get("attributes").and_then(|a| a.get("POSITION"));
            if let Some(index) = position
                .and_then(|v| v.as_u64())
                .filter(|&i| i as usize >= accessor_count || i > u64::from(u32::MAX))
            {
                return Err(GltfError::Validation {
                    file: file.to_string(),
                    path: format!("meshes[{m}].primitives[{p}].attributes.POSITION"),
                    message: format!(
                        "accessor {index} does not exist ({accessor_count} accessors)"
                    ),
                });
            }
        }
    }
    Ok(())
}

fn map_gltf_error(file: &str, e: gltf::Error) -> GltfError {
    match e {
        gltf::Error::Validation(errors) => {
            let (path, kind) = errors
                .first()
                .map(|(p, k)| (p.to_string(), format!("{k:?}")))
                .unwrap_or_default();
            let message = if errors.len() > 1 {
                format!("{kind} (and {} more problems)", errors.len() - 1)
            } else {
                kind
            };
            GltfError::Validation {
                file: file.to_string(),
                path,
                message,
            }
        }
        gltf::Error::Deserialize(e) => GltfError::Json {
            file: file.to_string(),
            message: e.to_string(),
        },
        other => GltfError::Buffer {
            file: file.to_string(),
            message: other.to_string(),
        },
    }
}

/// Parses and checks `bytes`; `base` resolves relative buffer URIs (none for slices).
pub(crate) fn load(file: &str, bytes: &[u8], base: Option<&Path>) -> Result<Loaded, GltfError> {
    let (json, blob) =
        if bytes.starts_with(GLB_MAGIC) || file.to_ascii_lowercase().ends_with(".glb") {
            split_glb(file, bytes)?
        } else {
            (bytes, None)
        };
    let json_err = |message: String| GltfError::Json {
        file: file.to_string(),
        message,
    };
    let mut value: serde_json::Value =
        serde_json::from_slice(json).map_err(|e| json_err(e.to_string()))?;
    patch_and_precheck(file, &mut value)?;
    let root: gltf::json::Root =
        serde_json::from_value(value).map_err(|e| json_err(e.to_string()))?;
    let scene_count = root.scenes.len();
    if let Some(scene) = root.scene.filter(|s| s.value() >= scene_count) {
        return Err(GltfError::UnresolvedScene {
            file: file.to_string(),
            scene: scene.value(),
            scene_count,
        });
    }
    let document = gltf::Document::from_json(root).map_err(|e| map_gltf_error(file, e))?;
    let parent = node_parents(file, &document)?;
    check_buffer_uris(file, &document)?;
    let buffers = gltf::import_buffers(&document, base, blob.map(<[u8]>::to_vec))
        .map_err(|e| map_gltf_error(file, e))?;
    Ok(Loaded {
        document,
        buffers,
        parent,
    })
}

/// The gltf crate unwraps the percent-decoding of relative buffer URIs, which panics when the
/// decoded bytes are not UTF-8 (found by the `gltf` fuzz target): refuse such URIs first.
fn check_buffer_uris(file: &str, document: &gltf::Document) -> Result<(), GltfError> {
    for (index, buffer) in document.as_json().buffers.iter().enumerate() {
        let Some(uri) = buffer.uri.as_deref() else {
            continue;
        };
        if uri.contains(':') {
            continue;
        }
        if String::from_utf8(percent_decode(uri.as_bytes())).is_err() {
            return Err(GltfError::Buffer {
                file: file.to_string(),
                message: format!(
                    "buffer {index}: uri '{uri}' does not percent-decode to UTF-8 text"
                ),
            });
        }
    }
    Ok(())
}

/// RFC 3986 percent-decoding; malformed escapes are kept as written.
fn percent_decode(bytes: &[u8]) -> Vec<u8> {
    let hex = |b: u8| (b as char).to_digit(16).map(|d| d as u8);
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let escaped = match (bytes[i], bytes.get(i + 1), bytes.get(i + 2)) {
            (b'%', Some(&h), Some(&l)) => hex(h).zip(hex(l)).map(|(h, l)| h * 16 + l),
            _ => None,
        };
        match escaped {
            Some(byte) => {
                out.push(byte);
                i += 3;
            }
            None => {
                out.push(bytes[i]);
                i += 1;
            }
        }
    }
    out
}

/// Each node's parent; fails on a node with two parents or a cycle.
fn node_parents(file: &str, document: &gltf::Document) -> Result<Vec<Option<usize>>, GltfError> {
    let nodes = &document.as_json().nodes;
    let mut parent: Vec<Option<usize>> = vec![None; nodes.len()];
    for (index, node) in nodes.iter().enumerate() {
        for child in node.children.iter().flatten() {
            let c = child.value();
            if c == index {
                return Err(GltfError::NodeCycle {
                    file: file.to_string(),
                    node: c,
                });
            }
            match parent.get(c).copied().flatten() {
                Some(first) => {
                    return Err(GltfError::NodeTwoParents {
                        file: file.to_string(),
                        node: c,
                        first,
                        second: index,
                    });
                }
                None => {
                    if let Some(slot) = parent.get_mut(c) {
                        *slot = Some(index);
                    }
                }
            }
        }
    }
    // With one parent each, a cycle shows as a walk up that meets its own path.
    let mut reaches_root = vec![false; nodes.len()];
    let mut on_path = vec![false; nodes.len()];
    for start in 0..nodes.len() {
        let mut path = Vec::new();
        let mut cursor = Some(start);
        while let Some(n) = cursor {
            if reaches_root.get(n).copied().unwrap_or(true) {
                break;
            }
            if on_path.get(n).copied().unwrap_or(false) {
                return Err(GltfError::NodeCycle {
                    file: file.to_string(),
                    node: n,
                });
            }
            if let Some(slot) = on_path.get_mut(n) {
                *slot = true;
            }
            path.push(n);
            cursor = parent.get(n).copied().flatten();
        }
        for n in path {
            if let Some(slot) = reaches_root.get_mut(n) {
                *slot = true;
            }
        }
    }
    Ok(parent)
}
